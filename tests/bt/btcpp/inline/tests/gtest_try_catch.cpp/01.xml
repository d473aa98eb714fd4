    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <TestA/>
            <TestB/>
            <TestC/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
