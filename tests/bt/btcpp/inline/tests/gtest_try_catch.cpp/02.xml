    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <AlwaysFailure/>
            <TestA/>
            <TestB/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
