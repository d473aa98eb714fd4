    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <TestA/>
            <TestB/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
